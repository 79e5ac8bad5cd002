// One 3D view: a canvas with its renderer, camera, orbit controls and lights, drawn on demand.
// Holds what is shown of a mesh (SurfaceMesh), feature markers with id labels, chain lines,
// and turns clicks into picks. Viewports can be linked so that orbiting one turns the other.

import {
	AmbientLight, Color, DirectionalLight, Group, Mesh, MeshBasicMaterial, PerspectiveCamera, Raycaster, Scene, SphereGeometry,
	Spherical, Vector2, Vector3, WebGLRenderer,
} from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';
import { Line2 } from 'three/examples/jsm/lines/Line2.js';
import { LineGeometry } from 'three/examples/jsm/lines/LineGeometry.js';
import { LineMaterial } from 'three/examples/jsm/lines/LineMaterial.js';

const PREFIX = 'Viewport: ';
const CLICK_SLOP = 5; // pixels a press may move and still count as a click

export class Viewport {

	constructor( container, { name = 'view', background = 0x1d2026 } = {} ) {

		this.name = name;
		this.container = container;
		this.canvas = document.createElement( 'canvas' );
		this.canvas.className = 'viewport-canvas';
		this.canvas.dataset.view = name;
		container.appendChild( this.canvas );
		this.labels = document.createElement( 'div' );
		this.labels.className = 'viewport-labels';
		container.appendChild( this.labels );
		this.renderer = new WebGLRenderer( { canvas: this.canvas, antialias: true, preserveDrawingBuffer: true } );
		this.renderer.setPixelRatio( Math.min( window.devicePixelRatio || 1, 2 ) );
		this.scene = new Scene();
		this.scene.background = new Color( background );
		this.camera = new PerspectiveCamera( 40, 1, 0.01, 1000 );
		this.camera.position.set( 0, 0, 3 );
		this.scene.add( new AmbientLight( 0xffffff, 0.9 ) );
		const key = new DirectionalLight( 0xffffff, 1.6 );
		key.position.set( 1, 2, 3 );
		this.camera.add( key );
		this.scene.add( this.camera );
		this.controls = new OrbitControls( this.camera, this.canvas );
		this.controls.enableDamping = false;
		this.controls.addEventListener( 'change', () => this._onControlsChange() );
		this.content = new Group();
		this.overlay = new Group();
		this.scene.add( this.content, this.overlay );
		this.surface = null;
		this.radius = 1;
		this.linked = [];
		this.linkEnabled = false;
		this._syncing = false;
		this._dirty = true;
		this._pickListeners = [];
		this._labelItems = [];
		this._downAt = null;
		this.canvas.addEventListener( 'pointerdown', ( e ) => {

			this._downAt = [ e.clientX, e.clientY ];

		} );
		this.canvas.addEventListener( 'pointerup', ( e ) => this._onPointerUp( e ) );
		// Hover: show which vertex a click would snap to.
		this.hoverLabel = document.createElement( 'div' );
		this.hoverLabel.className = 'hover-label';
		container.appendChild( this.hoverLabel );
		this._hoverAt = null;
		this.canvas.addEventListener( 'pointermove', ( e ) => {

			if ( e.buttons ) return;
			if ( ! this._hoverAt ) requestAnimationFrame( () => this._updateHover() );
			this._hoverAt = [ e.clientX, e.clientY ];

		} );
		this.canvas.addEventListener( 'pointerleave', () => {

			this.hoverLabel.textContent = '';

		} );
		this._resizeObserver = new ResizeObserver( () => this.resize() );
		this._resizeObserver.observe( container );
		this.resize();

	}

	/** fn( { vertexId, point, event, view } ) on a click that hits the surface. */
	onPick( fn ) {

		this._pickListeners.push( fn );
		return this;

	}

	setSurface( surface ) {

		if ( this.surface ) {

			this.content.remove( this.surface.mesh );
			this.surface.dispose();

		}

		this.surface = surface;
		if ( surface ) {

			this.content.add( surface.mesh );
			this.frame( surface.center, surface.radius );

		}

		this.clearOverlay();
		return this;

	}

	/** Points the camera at a sphere (centre, radius). */
	frame( center, radius ) {

		this.radius = radius;
		this.controls.target.copy( center );
		const dir = new Vector3( 0.35, 0.25, 1 ).normalize();
		this.camera.position.copy( center ).addScaledVector( dir, radius * 2.8 );
		this.camera.near = radius / 100;
		this.camera.far = radius * 100;
		this.camera.updateProjectionMatrix();
		this.controls.update();
		this.requestRender();
		return this;

	}

	/** Looks at the target from a direction (unit vector from target to camera). */
	lookFrom( direction ) {

		const d = new Vector3().fromArray( direction ).normalize();
		const dist = this.camera.position.distanceTo( this.controls.target );
		this.camera.position.copy( this.controls.target ).addScaledVector( d, dist );
		if ( Math.abs( d.y ) > 0.99 ) this.camera.up.set( 0, 0, - Math.sign( d.y ) );
		else this.camera.up.set( 0, 1, 0 );
		this.camera.lookAt( this.controls.target );
		this.controls.update();
		this._onControlsChange();
		return this;

	}

	link( other ) {

		if ( ! this.linked.includes( other ) ) this.linked.push( other );
		if ( ! other.linked.includes( this ) ) other.linked.push( this );
		return this;

	}

	setLinkEnabled( on ) {

		this.linkEnabled = on;
		for ( const v of this.linked ) v.linkEnabled = on;
		if ( on ) this._onControlsChange();
		return this;

	}

	/** Client (page) coordinates of a world point, and whether it is in front of the camera. */
	project( point ) {

		const p = point.clone().project( this.camera );
		const rect = this.canvas.getBoundingClientRect();
		return { x: rect.left + ( p.x + 1 ) / 2 * rect.width, y: rect.top + ( 1 - p.y ) / 2 * rect.height, inFront: p.z < 1 && p.z > - 1 };

	}

	/** Client coordinates of a vertex of the shown surface, or null when something hides it. */
	projectVertex( id ) {

		if ( ! this.surface ) return null;
		const p = this.surface.position( id );
		const s = this.project( p );
		if ( ! s.inFront ) return null;
		// Hidden when the first hit along the ray from the camera lies clearly in front of it.
		// (A ray through a vertex exactly may slip past its own triangles: that counts as visible.)
		const hit = this.raycast( s.x, s.y );
		const dist = this.camera.position.distanceTo( p );
		return ! hit || hit.distance >= dist - this.radius * 0.01 ? s : null;

	}

	/**
	 * Where to click so that the pick snaps to vertex `id`: a point a little inside one of its
	 * faces (clicking the vertex itself can graze past it). null when no such point is visible.
	 */
	clickPointForVertex( id ) {

		if ( ! this.projectVertex( id ) ) return null;
		const p = this.surface.position( id );
		const c = new Vector3();
		const toCam = new Vector3();
		let best = null, bestFacing = - Infinity;
		for ( const f of this.surface.facesAround( id ) ) {

			this.surface.faceCentroid( f, c );
			const q = p.clone().lerp( c, 0.2 );
			const s = this.project( q );
			const pick = this.pickAt( s.x, s.y );
			if ( ! pick || pick.vertexId !== id ) continue;
			toCam.subVectors( this.camera.position, q ).normalize();
			const facing = toCam.dot( this.surface.normal( id ) );
			if ( facing > bestFacing ) {

				bestFacing = facing;
				best = { x: s.x, y: s.y };

			}

		}

		return best;

	}

	raycast( clientX, clientY ) {

		if ( ! this.surface ) return null;
		const rect = this.canvas.getBoundingClientRect();
		const ndc = new Vector2( ( clientX - rect.left ) / rect.width * 2 - 1, - ( clientY - rect.top ) / rect.height * 2 + 1 );
		const ray = new Raycaster();
		ray.firstHitOnly = true;
		ray.setFromCamera( ndc, this.camera );
		const hits = ray.intersectObject( this.surface.mesh, false );
		return hits.length ? hits[ 0 ] : null;

	}

	pickAt( clientX, clientY ) {

		const hit = this.raycast( clientX, clientY );
		if ( ! hit ) return null;
		const { vertexId, point } = this.surface.snap( hit.faceIndex, hit.point );
		return { vertexId, point, faceIndex: hit.faceIndex, view: this };

	}

	// ---- overlay: features and chains ------------------------------------------------------

	clearOverlay() {

		for ( const o of [ ...this.overlay.children ] ) {

			this.overlay.remove( o );
			o.geometry && o.geometry.dispose();
			o.material && o.material.dispose();

		}

		this.labels.textContent = '';
		this._labelItems = [];
		this.requestRender();
		return this;

	}

	/** A feature marker at a vertex id, labelled with the feature index. */
	addFeatureMarker( vertexId, label, { color = 0xffcc33, selected = false, highlight = false } = {} ) {

		const p = this.surface.position( vertexId );
		const r = this.radius * ( selected || highlight ? 0.03 : 0.022 );
		const m = new Mesh( new SphereGeometry( r, 16, 12 ), new MeshBasicMaterial( { color: highlight ? 0xff2a2a : selected ? 0x66ddff : color, depthTest: true } ) );
		m.position.copy( p );
		m.renderOrder = 2;
		this.overlay.add( m );
		const el = document.createElement( 'div' );
		el.className = 'feature-label' + ( highlight ? ' highlight' : '' ) + ( selected ? ' selected' : '' );
		el.textContent = label;
		this.labels.appendChild( el );
		this._labelItems.push( { el, point: p.clone(), normal: this.surface.normal( vertexId ).clone() } );
		this.requestRender();
		return m;

	}

	/**
	 * A polyline on the surface through 3D points, drawn as a screen-space wide line lifted a
	 * little off the surface (along the vertex normals when `ids` gives the welded vertex ids).
	 */
	addPolyline( points, { color = 0xff5533, dashed = false, width = 2.5, ids = null } = {} ) {

		const lift = this.radius * 0.004;
		const arr = [];
		const n = new Vector3(), q = new Vector3();
		const surface = this.surface;
		points.forEach( ( p, k ) => {

			q.fromArray( p );
			const id = ids ? ids[ k ] : - 1;
			if ( surface && id >= 0 && id < surface.vertexCount ) surface.normal( id, n );
			else if ( surface ) n.subVectors( q, surface.center ).normalize();
			else n.set( 0, 0, 0 );
			q.addScaledVector( n, lift );
			arr.push( q.x, q.y, q.z );

		} );
		const g = new LineGeometry();
		g.setPositions( arr );
		const mat = new LineMaterial( { color, linewidth: width, dashed, dashSize: this.radius * 0.03, gapSize: this.radius * 0.02, depthTest: true } );
		const line = new Line2( g, mat );
		if ( dashed ) line.computeLineDistances();
		line.renderOrder = 1;
		this.overlay.add( line );
		this.requestRender();
		return line;

	}

	// ---- rendering ------------------------------------------------------------------------

	requestRender() {

		this._dirty = true;

	}

	resize() {

		const w = Math.max( 1, this.container.clientWidth ), h = Math.max( 1, this.container.clientHeight );
		this.renderer.setSize( w, h, false );
		this.canvas.style.width = w + 'px';
		this.canvas.style.height = h + 'px';
		this.camera.aspect = w / h;
		this.camera.updateProjectionMatrix();
		this.requestRender();

	}

	/** Renders when something changed; returns true when it drew. */
	render( force = false ) {

		if ( ! this._dirty && ! force ) return false;
		this._dirty = false;
		this.renderer.render( this.scene, this.camera );
		this._placeLabels();
		return true;

	}

	dispose() {

		this._resizeObserver.disconnect();
		this.setSurface( null );
		this.controls.dispose();
		this.renderer.dispose();
		this.canvas.remove();
		this.labels.remove();
		this.hoverLabel.remove();

	}

	_placeLabels() {

		const rect = this.canvas.getBoundingClientRect();
		const crect = this.container.getBoundingClientRect();
		const toCam = new Vector3();
		for ( const item of this._labelItems ) {

			const s = this.project( item.point );
			toCam.copy( this.camera.position ).sub( item.point );
			const facing = toCam.dot( item.normal ) > 0;
			item.el.style.display = s.inFront && facing ? '' : 'none';
			item.el.style.left = ( s.x - crect.left + 6 ) + 'px';
			item.el.style.top = ( s.y - crect.top - 18 ) + 'px';

		}

		return rect;

	}

	_updateHover() {

		const at = this._hoverAt;
		this._hoverAt = null;
		if ( ! at || ! this.surface ) return;
		const pick = this.pickAt( at[ 0 ], at[ 1 ] );
		this.hoverLabel.textContent = pick ? 'vertex ' + pick.vertexId : '';

	}

	_onPointerUp( e ) {

		if ( ! this._downAt || e.button !== 0 ) return;
		const moved = Math.hypot( e.clientX - this._downAt[ 0 ], e.clientY - this._downAt[ 1 ] );
		this._downAt = null;
		if ( moved > CLICK_SLOP ) return;
		const pick = this.pickAt( e.clientX, e.clientY );
		if ( ! pick ) return;
		for ( const fn of this._pickListeners ) fn( { ...pick, event: e } );

	}

	_onControlsChange() {

		this.requestRender();
		if ( ! this.linkEnabled || this._syncing ) return;
		const offset = new Vector3().subVectors( this.camera.position, this.controls.target );
		const sph = new Spherical().setFromVector3( offset );
		const scale = sph.radius / this.radius;
		for ( const other of this.linked ) {

			if ( ! other.linkEnabled ) continue;
			other._syncing = true;
			const o = new Vector3().setFromSpherical( new Spherical( scale * other.radius, sph.phi, sph.theta ) );
			other.camera.position.copy( other.controls.target ).add( o );
			other.camera.up.copy( this.camera.up );
			other.camera.lookAt( other.controls.target );
			other.controls.update();
			other.requestRender();
			other._syncing = false;

		}

	}

}

if ( typeof window !== 'undefined' && ! window.ResizeObserver ) throw new Error( PREFIX + 'this browser has no ResizeObserver' );
