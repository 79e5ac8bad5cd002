// The Feature net section: the feature pairs and chains picked on A and B (a FeatureFileBuilder,
// edited through a PickSession), the chain previews, the feature file's save and load, and the
// decomposition (its patches painted on both meshes). Emits
//   'change' ()  — the net (features, chains, options or trajectories) was edited
// (nothing listens yet; it is where keeping the net across reloads would hook in).

import { Vector3 } from 'three';
import { Emitter } from '../app/Emitter.js';
import { $, guarded, saveBlob } from '../app/dom.js';
import { patchColor } from '../view/SurfaceMesh.js';
import { paintPatches } from '../view/PatchPainter.js';
import { FeatureFileBuilder } from './FeatureFileBuilder.js';
import { PickSession } from './PickSession.js';

const SIDES = [ 'a', 'b' ];
const NO_HIGHLIGHT = () => ( { feature: - 1, patch: - 1 } );

export class NetEditor extends Emitter {

	/**
	 * @param api     the ApiClient (chain previews, decomposition)
	 * @param views   { a, b }: the Viewports of meshes A and B (picks come from them, the net is drawn on them)
	 * @param meshId  ( side ) => id of the mesh chosen for that side, or null
	 * @param report  { info( text ), warn( text ), error( e ), clear() }: messages on the page
	 */
	constructor( { api, views, meshId, report } ) {

		super();
		this.api = api;
		this.views = views;
		this.meshId = meshId;
		this.report = report;
		this.net = new FeatureFileBuilder();
		this.session = new PickSession( this.net );
		this.pathCache = { a: new Map(), b: new Map() }; // "from-to" -> { value: path | null, promise }
		this.decomposition = null;
		this.highlight = NO_HIGHLIGHT(); // the feature and patch an error named

	}

	// ---- edits ----------------------------------------------------------------------------

	setMode( mode ) {

		this.session.setMode( mode );
		this.net.setCompleteNet( mode === 'pairs' );
		this.redraw();
		this.emit( 'change' );
		return this;

	}

	setTool( tool ) {

		this.session.setTool( tool );
		this.redraw();
		return this;

	}

	/** A click on a vertex of side `side` ({ vertexId }), as the current tool and mode say. */
	pick( side, pick ) {

		try {

			const chainHit = this._chainAt( side, pick.vertexId );
			const result = this.session.pick( side, pick.vertexId, chainHit );
			this.decomposition = null;
			this.redraw();
			if ( result && result.message ) $( 'pick-hint' ).textContent = result.message + ' ' + this.session.hint();
			this.emit( 'change' );

		} catch ( e ) {

			this.report.error( e );

		}

	}

	finishChain() {

		try {

			this.session.finish();
			this.redraw();
			this.emit( 'change' );

		} catch ( e ) {

			this.report.error( e );

		}

	}

	/** Drops the pick waiting for its other end (Escape). */
	cancelPending() {

		this.session.cancelPending();
		this.redraw();

	}

	clear() {

		this.net.clear();
		this.session.reset();
		this.decomposition = null;
		this.highlight = NO_HIGHLIGHT();
		this.redraw();
		this.emit( 'change' );

	}

	/** Sets the trajectory of one feature (a tangent handle was dragged). */
	setTrajectory( feature, trajectory ) {

		this.net.setTrajectory( feature, trajectory );
		this.emit( 'change' );

	}

	/**
	 * Mesh `side` is now another mesh: its previews are stale and the decomposition is gone.
	 * (The net itself is kept.)
	 */
	meshChanged( side ) {

		this.pathCache[ side ].clear();
		this.decomposition = null;
		this.redraw();

	}

	// ---- the feature file -----------------------------------------------------------------

	/** Saves the net as features.json; returns its text. */
	save() {

		const text = JSON.stringify( this.net.toJSON(), null, 2 );
		saveBlob( new Blob( [ text ], { type: 'application/json' } ), 'features.json', 1000 );
		return text;

	}

	load( text ) {

		this.net.parse( text );
		// 3D points snap to the nearest vertex, as the engine does.
		for ( const f of this.net.features ) {

			if ( Array.isArray( f.a ) && this.views.a.surface ) f.a = this.views.a.surface.nearestVertex( f.a );
			if ( Array.isArray( f.b ) && this.views.b.surface ) f.b = this.views.b.surface.nearestVertex( f.b );

		}

		this.session.reset();
		this.decomposition = null;
		$( 'mode' ).querySelector( 'input[value="' + ( this.net.options.complete_net ? 'pairs' : 'single' ) + '"]' ).checked = true;
		this.session.setMode( this.net.options.complete_net ? 'pairs' : 'single' );
		this.redraw();
		this.report.info( 'Loaded ' + this.net.features.length + ' features, ' + this.net.edges().length + ' chains.' );
		this.emit( 'change' );

	}

	// ---- what other parts read ------------------------------------------------------------

	/**
	 * What a decomposition or job needs: { a, b } mesh ids and the feature file; or null, after
	 * saying what is missing.
	 */
	inputs() {

		if ( ! this.meshId( 'a' ) || ! this.meshId( 'b' ) ) {

			this.report.error( new Error( 'Choose or upload both meshes first.' ) );
			return null;

		}

		if ( this.net.features.length === 0 ) {

			this.report.error( new Error( 'Pick at least one feature pair (click a vertex on A, then on B).' ) );
			return null;

		}

		return { a: this.meshId( 'a' ), b: this.meshId( 'b' ), net: this.net.toJSON() };

	}

	/** The trajectories of the feature file (for PUT trajectories). */
	trajectories() {

		return this.net.toJSON().trajectories || [];

	}

	/**
	 * Feature ends for the morph view's tangent handles: A positions from mesh A, B positions from
	 * mesh B, with the trajectories' tangents; null while a mesh is missing.
	 */
	featureEnds() {

		const sa = this.views.a.surface, sb = this.views.b.surface;
		if ( ! sa || ! sb ) return null;
		const features = this.decomposition ? this.decomposition.features : this.net.features;
		const list = [];
		features.forEach( ( f, i ) => {

			if ( ! Number.isInteger( f.a ) || ! Number.isInteger( f.b ) ) return;
			const t = this.net.trajectories.get( i ) || {};
			list.push( { feature: i, a: sa.position( f.a ).toArray(), b: sb.position( f.b ).toArray(), tangent_a: t.tangent_a, tangent_b: t.tangent_b } );

		} );
		return list;

	}

	// ---- highlight ------------------------------------------------------------------------

	/** Highlights the feature or patch an error named ({ feature, patch }, -1 for none). */
	showNamed( named ) {

		this.highlight = named;
		this.redraw();

	}

	/** Drops the highlight without redrawing (the next redraw shows it gone). */
	resetHighlight() {

		this.highlight = NO_HIGHLIGHT();

	}

	// ---- decomposition --------------------------------------------------------------------

	async decompose() {

		this.report.clear();
		this.resetHighlight();
		const inputs = this.inputs();
		if ( ! inputs ) return null;
		try {

			const d = await this.api.decompose( inputs.a, inputs.b, inputs.net );
			this.decomposition = d;
			this.redraw();
			this.report.info( d.patches.length + ' patches (' + d.chains.length + ' chains' + ( d.chains.some( ( c ) => c.added ) ? ', ' + d.chains.filter( ( c ) => c.added ).length + ' added by completion' : '' ) + ') in ' + d.ms.toFixed( 1 ) + ' ms' );
			for ( const w of d.warnings ) this.report.warn( w );
			return d;

		} catch ( e ) {

			this.report.error( e );
			this.redraw();
			return null;

		}

	}

	// ---- drawing --------------------------------------------------------------------------

	/** Draws features, pending picks, chain previews (or the routed chains and patches). */
	redraw() {

		for ( const side of SIDES ) {

			const view = this.views[ side ];
			if ( ! view.surface ) continue;
			view.clearOverlay();
			if ( this.decomposition ) {

				view.surface.colorFaces( this._facePatches( side ), ( i ) => patchColor( i ), this.highlight.patch );
				for ( const c of this.decomposition.chains ) {

					view.addPolyline( c[ 'points_' + side ], { color: c.added ? 0x99ccff : 0xff3b2f, dashed: c.added, ids: c[ 'path_' + side ], width: 3 } );

				}

			} else {

				view.surface.resetColors();
				for ( const e of this.session.allEdges() ) this._drawPreview( side, e.from, e.to );

			}

			this.net.features.forEach( ( f, i ) => {

				if ( Number.isInteger( f[ side ] ) ) {

					view.addFeatureMarker( f[ side ], String( i ), { selected: this.session.selected === i, highlight: this.highlight.feature === i } );

				}

			} );
			const pending = this.session.pending;
			if ( pending && pending.side === side ) view.addFeatureMarker( pending.vertex, '?' + pending.vertex, { selected: true } );

		}

		this._renderFeatureList();
		$( 'pick-hint' ).textContent = this.session.hint();
		$( 'finish' ).disabled = ! this.session.canFinish();

	}

	/** Resolves when every requested chain preview has arrived. */
	async previewsSettled() {

		for ( ; ; ) {

			const pending = [ ...this.pathCache.a.values(), ...this.pathCache.b.values() ].filter( ( e ) => ! e.value );
			if ( ! pending.length ) return;
			await Promise.all( pending.map( ( e ) => e.promise ) );

		}

	}

	_chainAt( side, vertexId ) {

		// The chain whose preview path passes nearest to the vertex (for remove/split tools).
		const surface = this.views[ side ].surface;
		const p = surface.position( vertexId );
		let best = null, bestD = Infinity;
		for ( const e of this.net.edges() ) {

			const path = this._cachedPath( side, e.from, e.to );
			if ( ! path ) continue;
			path.points.forEach( ( q, k ) => {

				const d = p.distanceToSquared( new Vector3().fromArray( q ) );
				if ( d < bestD ) {

					bestD = d;
					best = { from: e.from, to: e.to, index: k, path, otherPath: this._cachedPath( side === 'a' ? 'b' : 'a', e.from, e.to ) };

				}

			} );

		}

		if ( ! best || Math.sqrt( bestD ) > this.views[ side ].radius * 0.08 ) return null;
		return best;

	}

	_pathKey( side, i, j ) {

		const f = this.net.features;
		return f[ i ][ side ] + '-' + f[ j ][ side ];

	}

	_cachedPath( side, i, j ) {

		const entry = this.pathCache[ side ].get( this._pathKey( side, i, j ) );
		return entry && entry.value ? entry.value : null;

	}

	_drawPreview( side, i, j ) {

		const f = this.net.features;
		if ( ! f[ i ] || ! f[ j ] ) return;
		const from = f[ i ][ side ], to = f[ j ][ side ];
		if ( ! Number.isInteger( from ) || ! Number.isInteger( to ) ) return;
		const key = from + '-' + to;
		let entry = this.pathCache[ side ].get( key );
		if ( ! entry ) {

			entry = { value: null, promise: null };
			entry.promise = this.api.path( this.meshId( side ), from, to ).then( ( p ) => {

				entry.value = p;
				this.redraw();

			} ).catch( ( e ) => {

				this.pathCache[ side ].delete( key );
				this.report.error( e );

			} );
			this.pathCache[ side ].set( key, entry );

		}

		if ( entry.value ) this.views[ side ].addPolyline( entry.value.points, { color: 0xff8844, ids: entry.value.vertices } );

	}

	/** Patch of every displayed face of one side, from the decomposition's chains (cached). */
	_facePatches( side ) {

		const d = this.decomposition;
		d._painted = d._painted || {};
		if ( ! d._painted[ side ] ) {

			const s = this.views[ side ].surface;
			const out = paintPatches( s.cornerIds, s.positions, d, side, { locateFace: ( p ) => s.locateFace( p ) } );
			if ( out.unmatched.length ) this.report.warn( 'Mesh ' + side.toUpperCase() + ': could not place patch' + ( out.unmatched.length > 1 ? 'es ' : ' ' ) + out.unmatched.join( ', ' ) + ' on the display mesh.' );
			d._painted[ side ] = out.facePatch;

		}

		return d._painted[ side ];

	}

	_renderFeatureList() {

		const list = $( 'feature-list' );
		list.textContent = '';
		this.net.features.forEach( ( f, i ) => {

			const li = document.createElement( 'li' );
			li.value = i;
			const chains = this.net.edges().filter( ( e ) => e.from === i || e.to === i ).length;
			li.textContent = 'A ' + JSON.stringify( f.a ) + ' ↔ B ' + JSON.stringify( f.b ) + ( chains ? ' · ' + chains + ' chain' + ( chains > 1 ? 's' : '' ) : '' );
			if ( this.session.selected === i ) li.className = 'selected';
			if ( this.highlight.feature === i ) li.className = 'highlight';
			list.appendChild( li );

		} );

	}

	// ---- controls -------------------------------------------------------------------------

	/** Listens to picks in the two views and to the section's radios, buttons and file input. */
	bindControls() {

		const guard = guarded( ( e ) => this.report.error( e ) );
		this.views.a.onPick( ( p ) => this.pick( 'a', p ) );
		this.views.b.onPick( ( p ) => this.pick( 'b', p ) );
		for ( const r of document.querySelectorAll( 'input[name="mode"]' ) ) r.addEventListener( 'change', () => this.setMode( r.value ) );
		for ( const r of document.querySelectorAll( 'input[name="tool"]' ) ) r.addEventListener( 'change', () => this.setTool( r.value ) );
		$( 'finish' ).addEventListener( 'click', () => this.finishChain() );
		$( 'clear-net' ).addEventListener( 'click', () => this.clear() );
		$( 'decompose' ).addEventListener( 'click', guard( () => this.decompose() ) );
		$( 'save-features' ).addEventListener( 'click', () => this.save() );
		$( 'load-features' ).addEventListener( 'change', guard( async ( e ) => {

			const file = e.target.files[ 0 ];
			e.target.value = '';
			if ( file ) this.load( await file.text() );

		} ) );
		return this;

	}

}
