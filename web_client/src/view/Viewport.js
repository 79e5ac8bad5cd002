// One 3D view: a canvas with its renderer, camera, orbit controls and lights, drawn on demand.
// Holds what is shown of a mesh (SurfaceMesh), feature markers with id labels, chain lines,
// and turns clicks into picks. Viewports can be linked so that orbiting one turns the other.

import {
	AmbientLight, BufferGeometry, Color, DirectionalLight, Float32BufferAttribute, Group, Line,
	LineBasicMaterial, Mesh, MeshBasicMaterial, PerspectiveCamera, Raycaster, Scene, SphereGeometry,
	Spherical, Vector2, Vector3, WebGLRenderer,
} from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';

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

	/** Client coordinates of a vertex of the shown surface, or null when it is hidden. */
	projectVertex( id ) {

		if ( ! this.surface ) return null;
		const p = this.surface.position( id );
		const s = this.project( p );
		if ( ! s.inFront ) return null;
		// visible when the first hit along the ray from the camera is at this vertex
		const hit = this.raycast( s.x, s.y );
		if ( ! hit ) return null;
		const tol = this.radius * 0.02;
		return hit.point.distanceTo( p ) <= tol ? s : null;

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

	/** A polyline on the surface through 3D points (lifted a little along the view). */
	addPolyline( points, { color = 0xff5533, dashed = false, opacity = 1 } = {} ) {

		const arr = [];
		for ( const p of points ) arr.push( p[ 0 ], p[ 1 ], p[ 2 ] );
		const g = new BufferGeometry();
		g.setAttribute( 'position', new Float32BufferAttribute( arr, 3 ) );
		const mat = new LineBasicMaterial( { color, transparent: opacity < 1 || dashed, opacity: dashed ? 0.6 : opacity, depthTest: true } );
		// polygonOffset does not apply to lines; draw lines slightly scaled out from the centre.
		const line = new Line( g, mat );
		const c = this.surface ? this.surface.center : new Vector3();
		line.position.copy( c ).multiplyScalar( - 0.004 );
		line.scale.setScalar( 1.004 );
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
